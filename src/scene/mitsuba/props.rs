//! An element's properties ("Scene format": "Properties" and "Transformations" of the
//! Mitsuba 3 documentation): the typed children `float`, `integer`, `boolean`, `string`,
//! `rgb`, `srgb` (0.6), `spectrum`, `blackbody` (0.6), `point`, `vector`, `transform`,
//! and named `texture`/`ref` children; everything else is a nested object. Each lookup
//! marks the property used, and what no lookup asked for is warned about with its line.
//!
//! Names are compared in Mitsuba 3's spelling: a 0.6 name in camel case (`toWorld`,
//! `fovAxis`, `intIOR`, `sampleCount`) is read as its snake-case twin (`to_world`, …).
//!
//! Transforms compose in the order written: each operation is applied after the ones
//! before it (`T = op · T`). `matrix` lists 16 (or 9) numbers row by row; `lookat` gives
//! the frame whose `+z` looks from `origin` at `target`, `+x = up × z`, as Mitsuba's
//! `Transform4f::look_at`.

use super::{Loader, Src};
use crate::math::Rgb;
use crate::util::error::{Error, Result};
use glam::{DMat3, DMat4, DVec3};
use roxmltree::Node;
use std::cell::Cell;

/// Tags that hold one value.
const VALUE_TAGS: &[&str] = &[
    "float",
    "integer",
    "boolean",
    "string",
    "rgb",
    "srgb",
    "spectrum",
    "blackbody",
    "point",
    "vector",
    "transform",
];

/// `toWorld` → `to_world`, `intIOR` → `int_ior`; snake case is left alone.
pub fn snake(name: &str) -> String {
    let mut out = String::with_capacity(name.len() + 4);
    let mut prev_lower = false;
    for c in name.chars() {
        if c.is_ascii_uppercase() && prev_lower {
            out.push('_');
        }
        prev_lower = c.is_ascii_lowercase() || c.is_ascii_digit();
        out.push(c.to_ascii_lowercase());
    }
    out
}

/// Numbers separated by commas and/or white space.
pub fn numbers(s: &str) -> Option<Vec<f64>> {
    s.split(|c: char| c == ',' || c.is_whitespace())
        .filter(|t| !t.is_empty())
        .map(|t| t.parse::<f64>().ok())
        .collect()
}

pub struct Prop<'a, 'i> {
    pub name: String,
    pub node: Node<'a, 'i>,
    used: Cell<bool>,
}

/// The properties and nested objects of one element.
pub struct Props<'a, 'i> {
    pub list: Vec<Prop<'a, 'i>>,
    /// Nested objects (`bsdf`, `emitter`, unnamed `ref`, `film`, …) in document order.
    pub objects: Vec<Node<'a, 'i>>,
}

impl<'a, 'i> Props<'a, 'i> {
    pub fn of(ld: &Loader, src: &Src, node: Node<'a, 'i>) -> Result<Props<'a, 'i>> {
        let mut list = Vec::new();
        let mut objects = Vec::new();
        for c in node.children().filter(Node::is_element) {
            let tag = c.tag_name().name();
            // A named `ref` is a property, except Mitsuba 3's `<ref name="bsdf" id=…>` (and
            // the like) of a shape, which names a nested object.
            let named = match tag {
                "texture" => c.has_attribute("name"),
                "ref" => c
                    .attribute("name")
                    .is_some_and(|n| !matches!(n, "bsdf" | "emitter" | "interior" | "exterior")),
                _ => false,
            };
            if VALUE_TAGS.contains(&tag) || named {
                let Some(name) = ld.attr(src, c, "name")? else {
                    return Err(src.error(c, format!("<{tag}> needs a name attribute")));
                };
                list.push(Prop {
                    name: snake(&name),
                    node: c,
                    used: Cell::new(false),
                });
            } else {
                objects.push(c);
            }
        }
        Ok(Props { list, objects })
    }

    /// The last property called `name` (later ones override), marked used.
    pub fn get(&self, name: &str) -> Option<Node<'a, 'i>> {
        let p = self.list.iter().rev().find(|p| p.name == name)?;
        p.used.set(true);
        Some(p.node)
    }

    /// Marks properties as accepted and deliberately unused.
    pub fn ignore(&self, names: &[&str]) {
        for p in &self.list {
            if names.contains(&p.name.as_str()) {
                p.used.set(true);
            }
        }
    }

    pub fn float(&self, ld: &Loader, src: &Src, name: &str) -> Result<Option<f64>> {
        let Some(n) = self.get(name) else {
            return Ok(None);
        };
        let v = ld.value(src, n)?;
        match numbers(&v).as_deref() {
            Some([x]) if x.is_finite() => Ok(Some(*x)),
            _ => Err(src.error(n, format!("{name}: {v:?} is not a finite number"))),
        }
    }

    pub fn float_or(&self, ld: &Loader, src: &Src, name: &str, default: f64) -> Result<f64> {
        Ok(self.float(ld, src, name)?.unwrap_or(default))
    }

    pub fn int(&self, ld: &Loader, src: &Src, name: &str) -> Result<Option<i64>> {
        let Some(n) = self.get(name) else {
            return Ok(None);
        };
        let v = ld.value(src, n)?;
        v.trim()
            .parse::<i64>()
            .map(Some)
            .map_err(|_| src.error(n, format!("{name}: {v:?} is not an integer")))
    }

    pub fn bool_or(&self, ld: &Loader, src: &Src, name: &str, default: bool) -> Result<bool> {
        let Some(n) = self.get(name) else {
            return Ok(default);
        };
        let v = ld.value(src, n)?;
        match v.trim() {
            "true" | "1" => Ok(true),
            "false" | "0" => Ok(false),
            _ => Err(src.error(n, format!("{name}: {v:?} is not true or false"))),
        }
    }

    pub fn string(&self, ld: &Loader, src: &Src, name: &str) -> Result<Option<String>> {
        match self.get(name) {
            Some(n) => Ok(Some(ld.value(src, n)?)),
            None => Ok(None),
        }
    }

    /// A `point` or `vector`: `x`, `y`, `z` attributes (0 when absent) or a `value`.
    pub fn vec3(&self, ld: &Loader, src: &Src, name: &str) -> Result<Option<DVec3>> {
        match self.get(name) {
            Some(n) => Ok(Some(xyz(ld, src, n, 0.0)?)),
            None => Ok(None),
        }
    }

    /// A `transform` property (identity when absent).
    pub fn transform(&self, ld: &Loader, src: &Src, name: &str) -> Result<DMat4> {
        match self.get(name) {
            Some(n) => transform(ld, src, n),
            None => Ok(DMat4::IDENTITY),
        }
    }

    /// Properties no lookup asked for, as `(node, name)`.
    pub fn unused(&self) -> impl Iterator<Item = &Prop<'a, 'i>> + '_ {
        self.list.iter().filter(|p| !p.used.get())
    }
}

/// A colour or spectrum value node as RGB (`rgb`, `srgb`, `spectrum`, `blackbody`,
/// `float`); `None` for a texture or reference (the caller's business).
pub fn colour(ld: &mut Loader, src: &Src, n: Node) -> Result<Option<Rgb>> {
    let tag = n.tag_name().name();
    let name = n.attribute("name").unwrap_or("?");
    let bad = |msg: String| src.error(n, format!("{name}: {msg}"));
    let rgb = match tag {
        "rgb" | "float" => {
            let v = ld.value(src, n)?;
            match numbers(&v).as_deref() {
                Some([x]) => Rgb::splat(*x as f32),
                Some([r, g, b]) => Rgb::new(*r as f32, *g as f32, *b as f32),
                _ => return Err(bad(format!("{v:?} is not one or three numbers"))),
            }
        }
        "srgb" => {
            let v = ld.value(src, n)?;
            let v = v.trim();
            let c = if let Some(hex) = v.strip_prefix('#') {
                let byte = |i: usize| {
                    hex.get(i..i + 2)
                        .and_then(|h| u8::from_str_radix(h, 16).ok())
                };
                match (hex.len(), byte(0), byte(2), byte(4)) {
                    (6, Some(r), Some(g), Some(b)) => Some([r, g, b].map(|x| f64::from(x) / 255.0)),
                    _ => None,
                }
            } else {
                match numbers(v).as_deref() {
                    Some([x]) => Some([*x; 3]),
                    Some([r, g, b]) => Some([*r, *g, *b]),
                    _ => None,
                }
            };
            let Some(c) = c else {
                return Err(bad(format!("{v:?} is not an sRGB colour")));
            };
            let lin = |x: f64| {
                if x <= 0.04045 {
                    x / 12.92
                } else {
                    ((x + 0.055) / 1.055).powf(2.4)
                }
            };
            Rgb::new(lin(c[0]) as f32, lin(c[1]) as f32, lin(c[2]) as f32)
        }
        "blackbody" => {
            let t = ld.attr(src, n, "temperature")?.unwrap_or_default();
            let t = t.trim().trim_end_matches('K').trim();
            let scale = match ld.attr(src, n, "scale")? {
                Some(s) => s.trim().parse::<f64>().unwrap_or(f64::NAN),
                None => 1.0,
            };
            let k = t.parse::<f64>().unwrap_or(f64::NAN);
            crate::scene::import::spectrum::blackbody(k)
                .ok_or_else(|| bad(format!("blackbody temperature {t:?} is invalid")))?
                * scale as f32
        }
        "spectrum" => {
            if n.has_attribute("filename") || n.has_attribute("type") {
                ld.imp
                    .approx(&src.at(n), "spectrum from a file or plug-in replaced by 1");
                return Ok(Some(Rgb::ONE));
            }
            let v = ld.value(src, n)?;
            if let Some([x]) = numbers(&v).as_deref() {
                Rgb::splat(*x as f32)
            } else {
                // "λ1:v1, λ2:v2, …"
                let pairs: Option<Vec<f64>> = v
                    .split(',')
                    .filter(|t| !t.trim().is_empty())
                    .map(|t| {
                        let (l, x) = t.split_once(':')?;
                        Some([l.trim().parse::<f64>().ok()?, x.trim().parse::<f64>().ok()?])
                    })
                    .collect::<Option<Vec<[f64; 2]>>>()
                    .map(|v| v.concat());
                pairs
                    .and_then(|p| crate::scene::import::spectrum::sampled(&p))
                    .ok_or_else(|| {
                        bad(format!(
                            "{v:?} is not a number or increasing wavelength:value pairs"
                        ))
                    })?
            }
        }
        _ => return Ok(None),
    };
    if !rgb.is_finite() {
        return Err(bad("is not finite".into()));
    }
    Ok(Some(rgb))
}

/// `x`, `y`, `z` attributes (each `default` when absent) or a `value` of three numbers.
fn xyz(ld: &Loader, src: &Src, n: Node, default: f64) -> Result<DVec3> {
    let tag = n.tag_name().name();
    if let Some(v) = ld.attr(src, n, "value")? {
        return match numbers(&v).as_deref() {
            Some([x, y, z]) if [x, y, z].iter().all(|v| v.is_finite()) => {
                Ok(DVec3::new(*x, *y, *z))
            }
            // `<scale value="2"/>`: uniform.
            Some([s]) if tag == "scale" && s.is_finite() => Ok(DVec3::splat(*s)),
            _ => Err(src.error(
                n,
                format!("<{tag}>: value {v:?} is not three finite numbers"),
            )),
        };
    }
    let mut out = [default; 3];
    for (k, a) in ["x", "y", "z"].iter().enumerate() {
        if let Some(v) = ld.attr(src, n, a)? {
            out[k] = v
                .trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| {
                    src.error(n, format!("<{tag}>: {a}={v:?} is not a finite number"))
                })?;
        }
    }
    Ok(DVec3::from_array(out))
}

/// A 3-vector attribute `key` (`origin`, `target`, `up` of `lookat`).
fn vec_attr(ld: &Loader, src: &Src, n: Node, key: &str) -> Result<DVec3> {
    let v = ld
        .attr(src, n, key)?
        .ok_or_else(|| src.error(n, format!("<lookat> needs {key}")))?;
    match numbers(&v).as_deref() {
        Some([x, y, z]) if [x, y, z].iter().all(|v| v.is_finite()) => Ok(DVec3::new(*x, *y, *z)),
        _ => Err(src.error(n, format!("<lookat>: {key} {v:?} is not three numbers"))),
    }
}

/// Mitsuba's `look_at`: columns `x = normalize(up × d)`, `y = d × x`, `z = d`, origin.
pub fn look_at(origin: DVec3, target: DVec3, up: DVec3) -> Option<DMat4> {
    let d = (target - origin).normalize_or_zero();
    let left = up.normalize_or_zero().cross(d).normalize_or_zero();
    if d == DVec3::ZERO || left == DVec3::ZERO {
        return None;
    }
    let new_up = d.cross(left);
    Some(DMat4::from_cols(
        left.extend(0.0),
        new_up.extend(0.0),
        d.extend(0.0),
        origin.extend(1.0),
    ))
}

/// A `<transform>` element: its operations composed in document order.
pub fn transform(ld: &Loader, src: &Src, node: Node) -> Result<DMat4> {
    let mut t = DMat4::IDENTITY;
    for c in node.children().filter(Node::is_element) {
        let tag = c.tag_name().name();
        let op = match tag {
            "translate" => DMat4::from_translation(xyz(ld, src, c, 0.0)?),
            "scale" => DMat4::from_scale(xyz(ld, src, c, 1.0)?),
            "rotate" => {
                let axis = xyz(ld, src, c, 0.0)?.normalize_or_zero();
                let angle = ld.attr(src, c, "angle")?.unwrap_or_else(|| "0".into());
                let angle = angle.trim().parse::<f64>().ok().filter(|a| a.is_finite());
                match (axis == DVec3::ZERO, angle) {
                    (false, Some(a)) => DMat4::from_axis_angle(axis, a.to_radians()),
                    _ => {
                        return Err(
                            src.error(c, "<rotate> needs a non-zero axis and a finite angle")
                        )
                    }
                }
            }
            "matrix" => {
                let v = ld.attr(src, c, "value")?.unwrap_or_default();
                match numbers(&v) {
                    // Row by row.
                    Some(m) if m.len() == 16 => DMat4::from_cols_slice(&m).transpose(),
                    Some(m) if m.len() == 9 => {
                        DMat4::from_mat3(DMat3::from_cols_slice(&m).transpose())
                    }
                    _ => return Err(src.error(c, "<matrix> needs 16 (or 9) numbers")),
                }
            }
            "lookat" | "lookAt" => look_at(
                vec_attr(ld, src, c, "origin")?,
                vec_attr(ld, src, c, "target")?,
                match ld.attr(src, c, "up")? {
                    Some(_) => vec_attr(ld, src, c, "up")?,
                    None => DVec3::Y,
                },
            )
            .ok_or_else(|| {
                src.error(
                    c,
                    "<lookat>: origin equals target, or up is parallel to the view",
                )
            })?,
            other => return Err(src.error(c, format!("unknown transform operation <{other}>"))),
        };
        t = op * t;
        if !t.is_finite() {
            return Err(src.error(c, "the transform is not finite"));
        }
    }
    Ok(t)
}

/// The error for an element with no `type` attribute.
pub fn need_type(src: &Src, n: Node) -> Error {
    src.error(
        n,
        format!("<{}> needs a type attribute", n.tag_name().name()),
    )
}
