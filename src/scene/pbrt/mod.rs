//! The pbrt-v4 scene importer ("pbrt-v4 File Format" documentation, pbrt.org): the
//! directives, the graphics state and its attribute stack, object instancing (flattened),
//! named materials and textures; shapes become the scene's triangles (`shapes`),
//! materials the Lambert + Phong family (`crate::scene::import::materials`), lights and
//! the camera the scene's (`options`, `crate::scene::import::lights`). PLY meshes load
//! in parallel once the file is parsed.
//!
//! Whatever cannot be represented exactly is a warning with its file and line
//! ([`crate::scene::Scene::warnings`]), and the approximations are summed up in one line;
//! whatever would make the scene wrong if skipped is an error. What pbrt-v4 refuses is
//! refused too: unknown directives, parameters and type names (warnings under
//! `--lenient`), scene description outside the world block, a file without one, nested
//! instances, undefined textures.
//!
//! The statements hand what they declare to the shared importer
//! (`crate::scene::import::Importer`: material, texture and light mapping, shape
//! placement, camera set-up and the scene's assembly), which the Mitsuba importer uses
//! too; what is pbrt's own (the directives, the attribute stack, named materials and
//! media, object instancing) is the `Parser`'s.

mod checks;
pub mod lexer;
mod media;
mod options;
mod shapes;

use crate::scene::import::materials::TexKind;
use crate::scene::import::params::{excerpt, Params};
use crate::scene::import::{At, Importer, Shape, State};
use crate::scene::{Material, Overrides, Scene};
use crate::util::error::{Error, Result};
use glam::{DMat4, DVec3};
use lexer::{Cursor, Tok};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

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

/// The pbrt-v4 parser: the shared [`Importer`] the statements hand their shapes,
/// materials, lights and camera to, and the state only pbrt's directives need.
pub(crate) struct Parser {
    pub(crate) imp: Importer,
    /// Unknown directives met in each file (by the file's path).
    unknown_directives: HashMap<PathBuf, usize>,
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
    /// The graphics states `AttributeBegin` saved.
    stack: Vec<State>,
    /// What the shapes added so far cost ([`Shape::cost`]).
    shape_cost: u64,
    /// The cost of each object's shapes, which each `ObjectInstance` adds again.
    object_costs: HashMap<String, u64>,
    /// The statement that pushed each entry of `stack`.
    stack_at: Vec<(String, At)>,
    in_world: bool,
    media: HashMap<String, media::MediumDef>,
}

impl Parser {
    /// A parser with nothing read yet.
    fn new() -> Parser {
        Parser {
            imp: Importer::new(),
            unknown_directives: HashMap::new(),
            named_materials: HashMap::new(),
            pending_materials: HashMap::new(),
            interface_slots: Vec::new(),
            coordinate_systems: HashMap::new(),
            objects: HashMap::new(),
            object: None,
            stack: Vec::new(),
            shape_cost: 0,
            object_costs: HashMap::new(),
            stack_at: Vec::new(),
            in_world: false,
            media: HashMap::new(),
        }
    }

    fn apply(&mut self, m: DMat4, c: &Cursor) -> Result<()> {
        let ctm = self.imp.state.ctm * m;
        if !ctm.is_finite() {
            return Err(c.error("transform is not finite"));
        }
        self.imp.state.ctm = ctm;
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
                if let Err(r) = crate::util::input::regular_file(&file) {
                    if self.imp.strict {
                        return Err(Error::input(
                            &at.0,
                            Some(at.1),
                            format!("{name} '{}': {r} (--strict)", file.display()),
                        ));
                    }
                    self.imp.warn(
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
                    self.imp.state.ctm = DMat4::IDENTITY;
                }
                self.apply(m, c)?;
            }
            "Identity" => self.imp.state.ctm = DMat4::IDENTITY,
            "CoordinateSystem" => {
                let n = c.string("a name")?;
                self.coordinate_systems.insert(n, self.imp.state.ctm);
            }
            "CoordSysTransform" => {
                let n = c.string("a name")?;
                match self.coordinate_systems.get(&n) {
                    Some(m) => self.imp.state.ctm = *m,
                    None => self.imp.warn(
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
                self.stack.push(self.imp.state.clone());
                self.stack_at.push((name.to_string(), at.clone()));
            }
            "AttributeEnd" | "TransformEnd" => {
                let Some(s) = self.stack.pop() else {
                    return Err(c.error(format!("{name} without a matching begin")));
                };
                self.stack_at.pop();
                if name == "TransformEnd" {
                    self.imp.state.ctm = s.ctm;
                } else {
                    self.imp.state = s;
                }
            }
            "ReverseOrientation" => self.imp.state.reverse = !self.imp.state.reverse,
            "WorldBegin" => {
                if self.in_world {
                    return Err(c.error("a second WorldBegin"));
                }
                self.in_world = true;
                if self.imp.options.camera.is_none() {
                    // pbrt-v4's default camera: perspective, fov 90, at the origin.
                    self.imp.state.ctm = DMat4::IDENTITY;
                    self.option("Camera", "perspective", &Params::default(), &at)?;
                }
                // pbrt-v4 resets the transform; the camera's mirror (see `build`) is the
                // world's first transform so that the image is not flipped.
                self.coordinate_systems
                    .insert("world".into(), self.imp.options.mirror);
                self.imp.state.ctm = self.imp.options.mirror;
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
                self.stack.push(self.imp.state.clone());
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
                    self.imp.state = s;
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
                if self.imp.shapes.len().saturating_add(shapes.len()) > MAX_SHAPES {
                    return Err(c.error(format!("more than {MAX_SHAPES} shapes after instancing")));
                }
                let cost = self.object_costs.get(&n).copied().unwrap_or(0);
                self.reserve_shapes(cost, &at)?;
                let Some(shapes) = self.objects.get(&n) else {
                    return Ok(None);
                };
                let ctm = self.imp.state.ctm;
                let placed: Vec<Shape> = shapes
                    .iter()
                    .map(|s| Shape {
                        ctm: ctm * s.ctm,
                        ..s.clone()
                    })
                    .collect();
                self.imp.shapes.extend(placed);
            }
            "Camera" | "Film" | "Sampler" | "Integrator" => {
                let ty = c.string("a type")?;
                let ps = self.params(c)?;
                self.option(name, &ty, &ps, &at)?;
                self.imp
                    .report_unused(&ps, &at, &format!("{name} {}", excerpt(&ty)))?;
            }
            "MakeNamedMedium" => {
                let n = c.string("a medium name")?;
                let ps = self.params(c)?;
                self.make_medium(&n, &ps, &at)?;
            }
            "PixelFilter" | "Accelerator" | "ColorSpace" => {
                let what = c.string("a name")?;
                let _ = self.params(c)?;
                self.imp
                    .warn(&at, at.1, format!("{name} {} ignored", excerpt(&what)));
            }
            "Option" => {
                // `Option "type name" value`: a one-parameter list.
                let ps = self.params(c)?;
                for p in &ps.list {
                    let what = excerpt(&format!("{} {}", p.ty, p.name));
                    self.imp.warn(&at, p.line, format!("Option {what} ignored"));
                }
            }
            "MediumInterface" => {
                // `MediumInterface "inside" "outside"`, or one name for both.
                let mut names = Vec::new();
                while matches!(c.peek()?, Some(Tok::Str(s)) if !s.contains(' ')) && names.len() < 2
                {
                    names.push(c.string("a medium name")?);
                }
                self.imp.state.outside = names.last().cloned().filter(|n| !n.is_empty());
                if self.in_world {
                    self.imp.warn(&at, at.1, "MediumInterface of shapes ignored (media bounded by shapes are not imported)");
                }
            }
            "AttributeShape" => {
                let _ = self.params(c)?;
                self.imp.warn(&at, at.1, format!("{name} ignored"));
            }
            "TransformTimes" => {
                c.numbers(2, name)?;
                self.imp.warn(
                    &at,
                    at.1,
                    "TransformTimes ignored (no motion blur from pbrt files)",
                );
            }
            "ActiveTransform" => {
                c.bump()?;
                self.imp.warn(
                    &at,
                    at.1,
                    "ActiveTransform ignored (no motion blur from pbrt files)",
                );
            }
            "Attribute" => {
                let target = c.string("a target")?;
                let _ = self.params(c)?;
                self.imp
                    .warn(&at, at.1, format!("Attribute {} ignored", excerpt(&target)));
            }
            "Material" => {
                let ty = c.string("a material type")?;
                let ps = self.params(c)?;
                self.imp.state.material = self.imp.material(&ty, &ty, &ps, &at)?;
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
                    self.imp.unknown(
                        &at,
                        at.1,
                        format!("named material {} redefined", excerpt(&n)),
                    )?;
                }
                let m = self.imp.material(&ty, &n, &ps, &at)?;
                if let Some((slot, _)) = self.pending_materials.remove(&n) {
                    match m {
                        Some(i) => {
                            let made = self.imp.data.materials[i as usize].clone();
                            self.imp.data.materials[slot as usize] = made;
                        }
                        None => self.interface_slots.push(slot),
                    }
                }
                self.named_materials.insert(n, m);
            }
            "NamedMaterial" => {
                let n = c.string("a material name")?;
                self.imp.state.material =
                    match (self.named_materials.get(&n), self.pending_materials.get(&n)) {
                        (Some(m), _) => *m,
                        (None, Some((slot, _))) => Some(*slot),
                        // Made further on, or never (an error once every file is read): a
                        // slot that `MakeNamedMaterial` fills.
                        (None, None) => {
                            let slot = self.imp.data.materials.len() as u32;
                            self.imp.data.materials.push(Material::default_named(&n));
                            self.pending_materials.insert(n, (slot, at.clone()));
                            Some(slot)
                        }
                    };
            }
            "Texture" => {
                let n = c.string("a texture name")?;
                let ty = c.string("a texture type (\"spectrum\" or \"float\")")?;
                self.imp
                    .known_type(&at, "texture value", &ty, &["spectrum", "float"])?;
                let kind = if ty == "float" {
                    TexKind::Float
                } else {
                    TexKind::Spectrum
                };
                let class = c.string("a texture class")?;
                let ps = self.params(c)?;
                self.imp.defining_texture = true;
                let made = self.imp.texture(&n, kind, &class, &ps, &at);
                self.imp.defining_texture = false;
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
                self.imp.light(&ty, &ps, &at)?;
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
                self.imp
                    .unknown(&at, at.1, format!("unknown directive {}", excerpt(other)))?;
                // Skip what follows up to the next directive.
                while matches!(c.peek()?, Some(t) if !matches!(t, Tok::Word(_))) {
                    c.bump()?;
                }
            }
        }
        Ok(None)
    }
}

impl Parser {
    /// Reads the pbrt file `file` once its size, with what the parse holds already, has
    /// been checked against memory.
    fn read_file(&mut self, file: &Path) -> Result<String> {
        let len = crate::util::input::check(file)?;
        let name = file
            .file_name()
            .unwrap_or(file.as_os_str())
            .to_string_lossy();
        self.imp
            .reserve_parse(&format!("pbrt file {name}"), len, file)?;
        crate::util::input::read_to_string(file)
    }
}

/// A parser for a pbrt-v4 file under the command line's `ov`.
fn parser(ov: &Overrides) -> Parser {
    let mut p = Parser::new();
    p.imp.strict = ov.strict;
    p.imp.unknown_is_error = !ov.lenient;
    p
}

/// Reads the pbrt-v4 scene file `path` (and the files it includes) into a scene. Each
/// file's size is checked against memory before the file is read.
pub fn read(path: &Path, ov: &Overrides) -> Result<Scene> {
    let mut p = parser(ov);
    let text = p.read_file(path)?;
    run(p, path, text, ov)
}

/// [`read`] of the pbrt-v4 scene `text` of `path`, already read.
pub fn load(path: &Path, text: String, ov: &Overrides) -> Result<Scene> {
    run(parser(ov), path, text, ov)
}

fn run(mut p: Parser, path: &Path, text: String, ov: &Overrides) -> Result<Scene> {
    let mut includes = 0;
    p.imp.held = text.len() as u64;
    let mut cursors = vec![Cursor::new(path.to_path_buf(), text)];
    while let Some(mut c) = cursors.pop() {
        let Some(tok) = c.bump()? else {
            p.imp.held = p.imp.held.saturating_sub(c.text_len() as u64);
            continue;
        };
        let Tok::Word(name) = tok else {
            return Err(c.error(format!("expected a directive, got {}", describe(&tok))));
        };
        let include = p.directive(&name, &mut c)?;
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
            let text = p.read_file(&file).map_err(|e| match e {
                Error::Input { .. } => here(&cursors, format!("Include: {e}")),
                other => other,
            })?;
            p.imp.held = p.imp.held.saturating_add(text.len() as u64);
            p.imp.data.files.push(file.clone());
            cursors.push(Cursor::new(file, text));
        }
    }
    if !p.in_world {
        return Err(Error::input(
            path,
            None,
            "the scene ends before WorldBegin (pbrt-v4 needs a world block)",
        ));
    }
    // An unclosed `ObjectBegin` is on the stack too: the innermost unclosed block is named.
    if let Some((name, at)) = p.stack_at.last() {
        let end = name.replace("Begin", "End");
        return Err(Error::input(
            &at.0,
            Some(at.1),
            format!("{name} without {end} (missing {end} at the end of the scene)"),
        ));
    }
    p.imp.check_textures()?;
    p.check_materials()?;
    p.imp.place_shapes(path)?;
    let medium = p.camera_medium();
    p.imp.assemble(path, ov, medium)
}
