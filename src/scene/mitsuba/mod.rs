//! The Mitsuba scene importer, versions 3 and 0.6 ("Scene format" chapter of the Mitsuba 3
//! documentation, mitsuba.readthedocs.io; the 0.6 spellings from the Mitsuba 0.6 manual).
//! The XML is read by `roxmltree`; `<default>` values and `$name` substitution,
//! `<include>` (relative to the including file), `id`/`<ref>` and `<alias>` are handled
//! here, properties and transforms in `props`, BSDFs and textures in `bsdf`, shapes
//! in `shapes`, emitters, the sensor and the integrator in `emitters`.
//!
//! The scene is assembled by the pbrt importer's machinery
//! (`crate::scene::import::Importer`): BSDFs become pbrt material parameters mapped onto
//! the Lambert + Phong family with the same approximations and warnings, lights pbrt
//! light parameters, shapes its placed shapes. What cannot be represented exactly is a
//! warning naming the file and line; what would make the scene wrong if skipped (a missing
//! mesh, malformed XML or values, an undefined `$name` or `ref`, an id given twice) is an
//! error.

mod bsdf;
mod emitters;
mod props;
mod shapes;

use crate::scene::import::params::Params;
use crate::scene::import::{At, Importer};
use crate::scene::{Overrides, Scene};
use crate::util::error::{Error, Result};
use glam::DMat4;
use roxmltree::{Document, Node, ParsingOptions};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Deepest `<include>` nesting, and most includes in one scene.
const MAX_INCLUDE_DEPTH: usize = 32;
const MAX_INCLUDES: usize = 10_000;
/// Deepest nesting of objects inside objects (`twosided` of `mask` of …).
const MAX_NESTING: usize = 64;
/// Most XML nodes in one file.
const MAX_XML_NODES: u32 = 20_000_000;

/// One parsed XML file: where it is and its tree (for line numbers).
pub struct Src<'a, 'i> {
    pub path: &'a Path,
    pub doc: &'a Document<'i>,
}

impl Src<'_, '_> {
    pub fn line(&self, n: Node) -> usize {
        self.doc.text_pos_at(n.range().start).row as usize
    }

    pub fn at(&self, n: Node) -> At {
        (self.path.to_path_buf(), self.line(n))
    }

    pub fn error(&self, n: Node, msg: impl Into<String>) -> Error {
        Error::input(self.path, Some(self.line(n)), msg)
    }

    /// `file` relative to this file's directory.
    pub fn relative(&self, file: &str) -> PathBuf {
        self.path.parent().unwrap_or(Path::new(".")).join(file)
    }
}

/// What an `id` names.
#[derive(Clone, Debug)]
enum Object {
    /// A BSDF as a material index; `None` for `null` (the shape is not rendered).
    Bsdf(Option<u32>),
    /// A texture, by its name in the importer's texture table.
    Texture(String),
    /// Anything else (shapes, emitters, media): kept to tell "unsupported" from "undefined".
    Other(String),
}

/// A light read from the file, placed once the camera (and its mirror) is known.
struct Light {
    ty: String,
    params: Params,
    to_world: DMat4,
    at: At,
}

/// The importer's state while reading the files.
pub(crate) struct Loader {
    imp: Importer,
    /// Major version from `<scene version=…>`: 0 for 0.x, 3 otherwise.
    version: u32,
    defaults: HashMap<String, String>,
    ids: HashMap<String, Object>,
    /// Where each `id` (and alias name) was first given: a second use is an error.
    id_places: HashMap<String, At>,
    lights: Vec<Light>,
    envmap: Option<emitters::EnvMap>,
    includes: usize,
    depth: usize,
    /// The default BSDF (diffuse, reflectance 0.5), made on first use.
    default_bsdf: Option<u32>,
    textures: usize,
    sensor_seen: bool,
}

impl Loader {
    fn new() -> Loader {
        Loader {
            imp: Importer::new(),
            version: 3,
            defaults: HashMap::new(),
            ids: HashMap::new(),
            id_places: HashMap::new(),
            lights: Vec::new(),
            envmap: None,
            includes: 0,
            depth: 0,
            default_bsdf: None,
            textures: 0,
            sensor_seen: false,
        }
    }

    /// An attribute with `$name` parameters substituted.
    pub fn attr(&self, src: &Src, n: Node, key: &str) -> Result<Option<String>> {
        let Some(v) = n.attribute(key) else {
            return Ok(None);
        };
        if !v.contains('$') {
            return Ok(Some(v.to_string()));
        }
        let mut out = String::with_capacity(v.len());
        let mut rest = v;
        while let Some(i) = rest.find('$') {
            out.push_str(&rest[..i]);
            let tail = &rest[i + 1..];
            let len = tail
                .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .unwrap_or(tail.len());
            let name = &tail[..len];
            match self.defaults.get(name) {
                Some(val) if !name.is_empty() => out.push_str(val),
                _ => {
                    return Err(src.error(
                        n,
                        format!("{key}={v:?}: parameter ${name} has no <default> value"),
                    ))
                }
            }
            rest = &tail[len..];
        }
        out.push_str(rest);
        Ok(Some(out))
    }

    /// The `value` attribute, required.
    pub fn value(&self, src: &Src, n: Node) -> Result<String> {
        self.attr(src, n, "value")?.ok_or_else(|| {
            src.error(
                n,
                format!("<{} name=…> needs a value attribute", n.tag_name().name()),
            )
        })
    }

    /// Warns about the properties no lookup used and the nested objects not consumed.
    fn report(&mut self, src: &Src, p: &props::Props, what: &str) {
        let unused: Vec<(At, String)> = p
            .unused()
            .map(|q| (src.at(q.node), q.name.clone()))
            .collect();
        for (at, name) in unused {
            self.imp.warn(
                &at,
                at.1,
                format!("{what}: unknown or unused property \"{name}\" ignored"),
            );
        }
    }

    /// Warns about a nested object that `what` does not take.
    fn stray(&mut self, src: &Src, n: Node, what: &str) {
        let at = src.at(n);
        self.imp.warn(
            &at,
            at.1,
            format!("{what}: nested <{}> ignored", n.tag_name().name()),
        );
    }

    /// The `type`, place and properties of an element that takes no nested objects (each
    /// one is warned about).
    fn leaf<'a, 'i>(
        &mut self,
        src: &Src,
        n: Node<'a, 'i>,
        what: &str,
    ) -> Result<(String, At, props::Props<'a, 'i>)> {
        let ty = self
            .attr(src, n, "type")?
            .ok_or_else(|| props::need_type(src, n))?;
        let p = props::Props::of(self, src, n)?;
        for o in &p.objects {
            self.stray(src, *o, &format!("{what} {ty:?}"));
        }
        Ok((ty, src.at(n), p))
    }

    /// The object `<ref id=…>` names, or an error naming the line.
    fn reference(&self, src: &Src, n: Node) -> Result<Object> {
        let id = self.attr(src, n, "id")?.unwrap_or_default();
        self.ids
            .get(&id)
            .cloned()
            .ok_or_else(|| src.error(n, format!("<ref id=\"{id}\">: nothing has that id")))
    }

    fn nest(&mut self, src: &Src, n: Node) -> Result<()> {
        self.depth += 1;
        if self.depth > MAX_NESTING {
            return Err(src.error(n, format!("objects nested deeper than {MAX_NESTING}")));
        }
        Ok(())
    }

    /// Claims `id` for the element `n`: an id names one object, so a second element with
    /// the same id is an error naming both places (Mitsuba 3 refuses it alike).
    fn claim(&mut self, src: &Src, n: Node, id: &str) -> Result<()> {
        let at = src.at(n);
        if let Some(first) = self.id_places.get(id) {
            let place = if first.0 == at.0 {
                format!("line {}", first.1)
            } else {
                format!("{}:{}", first.0.display(), first.1)
            };
            return Err(src.error(
                n,
                format!(
                    "<{}>: id \"{id}\" is already used at {place}",
                    n.tag_name().name()
                ),
            ));
        }
        self.id_places.insert(id.to_string(), at);
        Ok(())
    }

    /// Claims the ids of the object `n` and of every object nested in it (`ref` and
    /// `alias` only name ids, they do not define them).
    fn claim_ids(&mut self, src: &Src, n: Node) -> Result<()> {
        for d in n.descendants().filter(Node::is_element) {
            if d.tag_name().name() == "ref" {
                continue;
            }
            if let Some(id) = self.attr(src, d, "id")? {
                self.claim(src, d, &id)?;
            }
        }
        Ok(())
    }

    fn register(&mut self, src: &Src, n: Node, obj: Object) -> Result<()> {
        if let Some(id) = self.attr(src, n, "id")? {
            self.ids.insert(id, obj);
        }
        Ok(())
    }

    /// The children of a `<scene>` element (of the top file or an included one).
    fn scene(&mut self, src: &Src, root: Node) -> Result<()> {
        for n in root.children().filter(Node::is_element) {
            let tag = n.tag_name().name();
            if !matches!(tag, "default" | "include" | "alias" | "path") {
                self.claim_ids(src, n)?;
            }
            match tag {
                "default" => {
                    let (Some(name), Some(value)) =
                        (n.attribute("name"), self.attr(src, n, "value")?)
                    else {
                        return Err(src.error(n, "<default> needs name and value"));
                    };
                    // The first definition wins (a command line's would come first).
                    self.defaults.entry(name.to_string()).or_insert(value);
                }
                "include" => self.include(src, n)?,
                "alias" => {
                    let (id, r#as) = (self.attr(src, n, "id")?, self.attr(src, n, "as")?);
                    let (Some(id), Some(r#as)) = (id, r#as) else {
                        return Err(src.error(n, "<alias> needs id and as"));
                    };
                    let Some(obj) = self.ids.get(&id).cloned() else {
                        return Err(
                            src.error(n, format!("<alias id=\"{id}\">: nothing has that id"))
                        );
                    };
                    self.claim(src, n, &r#as)?;
                    self.ids.insert(r#as, obj);
                }
                "bsdf" => {
                    let m = self.bsdf(src, n)?;
                    if !n.has_attribute("id") {
                        let at = src.at(n);
                        self.imp.warn(
                            &at,
                            at.1,
                            "<bsdf> without an id cannot be referenced: ignored",
                        );
                    }
                    self.register(src, n, Object::Bsdf(m))?;
                }
                "texture" => {
                    let t = self.texture(src, n)?;
                    self.register(src, n, Object::Texture(t))?;
                }
                "shape" => self.shape(src, n)?,
                "emitter" => self.emitter(src, n)?,
                "sensor" => self.sensor(src, n)?,
                "integrator" => self.integrator(src, n)?,
                "medium" | "phase" | "volume" => {
                    let at = src.at(n);
                    self.imp
                        .approx(&at, format!("<{tag}> unsupported: ignored (no participating media from Mitsuba files)"));
                    self.register(src, n, Object::Other(tag.into()))?;
                }
                "path" => {
                    let at = src.at(n);
                    self.imp.warn(
                        &at,
                        at.1,
                        "<path> ignored: files are found relative to the scene file",
                    );
                }
                other => {
                    let at = src.at(n);
                    self.imp
                        .warn(&at, at.1, format!("unknown element <{other}> ignored"));
                }
            }
        }
        Ok(())
    }

    /// `<include filename=…>`: the included file's `<scene>` children, read in place.
    fn include(&mut self, src: &Src, n: Node) -> Result<()> {
        let Some(f) = self.attr(src, n, "filename")? else {
            return Err(src.error(n, "<include> needs a filename"));
        };
        let file = src.relative(&f);
        if let Err(r) = crate::util::input::regular_file(&file) {
            return Err(src.error(n, format!("<include> '{}': {r}", file.display())));
        }
        self.includes += 1;
        self.depth += 1;
        if self.depth > MAX_INCLUDE_DEPTH || self.includes > MAX_INCLUDES {
            return Err(src.error(
                n,
                format!("<include> nested deeper than {MAX_INCLUDE_DEPTH}, or more than {MAX_INCLUDES} in all (a cycle?)"),
            ));
        }
        let text = crate::util::input::read_to_string(&file)?;
        self.imp.data.files.push(file.clone());
        let doc = parse(&file, &text)?;
        let inner = Src {
            path: &file,
            doc: &doc,
        };
        let root = doc.root_element();
        if root.tag_name().name() != "scene" {
            return Err(inner.error(root, "an included file's root must be <scene>"));
        }
        self.scene(&inner, root)?;
        self.depth -= 1;
        Ok(())
    }
}

/// What `e` says without its location, for a message that names the file as the scene
/// wrote it (an error of a file's own content keeps its file and line).
pub fn reason(e: &Error) -> String {
    match e {
        Error::Input { location, message } if location.line.is_none() => message.clone(),
        other => other.to_string(),
    }
}

/// Parses XML text; errors name the file and line.
fn parse<'i>(path: &Path, text: &'i str) -> Result<Document<'i>> {
    let opts = ParsingOptions {
        allow_dtd: false,
        nodes_limit: MAX_XML_NODES,
        ..ParsingOptions::default()
    };
    Document::parse_with_options(text, opts).map_err(|e| {
        Error::input(
            path,
            Some(e.pos().row as usize),
            format!("malformed XML: {e}"),
        )
    })
}

/// Reads the Mitsuba scene `text` of `path` (and what it includes) into a scene.
pub fn load(path: &Path, text: &str, ov: &Overrides) -> Result<Scene> {
    let doc = parse(path, text)?;
    let src = Src { path, doc: &doc };
    let root = doc.root_element();
    if root.tag_name().name() != "scene" {
        return Err(src.error(root, "the root element must be <scene>"));
    }
    let mut ld = Loader::new();
    ld.imp.strict = ov.strict;
    match root.attribute("version") {
        Some(v) if v.trim().starts_with("0.") => ld.version = 0,
        Some(v)
            if v.trim()
                .split('.')
                .next()
                .is_some_and(|m| m.parse::<u32>().is_ok()) => {}
        Some(v) => return Err(src.error(root, format!("<scene version={v:?}> is not a version"))),
        None => {
            let at = src.at(root);
            ld.imp
                .warn(&at, at.1, "<scene> has no version: read as Mitsuba 3");
        }
    }
    ld.scene(&src, root)?;
    if !ld.sensor_seen {
        // Mitsuba's default sensor: perspective, at the origin looking along +z.
        let at = src.at(root);
        ld.imp.warn(&at, at.1, "the scene has no <sensor>: a default perspective camera (fov 39.6° along x, at the origin, looking along +z) is used");
        ld.default_sensor(&at)?;
    }
    ld.finish(path, ov)
}
