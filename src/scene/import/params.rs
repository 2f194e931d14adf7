//! Parameter lists, the currency between a scene format and the shared importer
//! (`super::Importer`): typed, named values as pbrt-v4 writes them (`"float fov" 45`),
//! parsed from a pbrt file by its lexer or built by the Mitsuba importer from its
//! properties.
//!
//! Every lookup marks a parameter used; what no lookup touched is reported as unknown by
//! `super::Importer::report_unused` (pbrt-v4 refuses unused parameters).

use std::cell::Cell;

/// Most characters of user text quoted in a message.
const EXCERPT_CHARS: usize = 40;

/// `s` as a message may quote it: in double quotes, at most `EXCERPT_CHARS` characters
/// (then `…`), with quotes, backslashes, control and bidirectional-formatting characters
/// escaped, so that a message can neither copy a file it was given into a log nor
/// rewrite the terminal it is printed on.
pub fn excerpt(s: &str) -> String {
    let mut out = String::with_capacity(s.len().min(4 * EXCERPT_CHARS) + 2);
    out.push('"');
    for (i, ch) in s.chars().enumerate() {
        if i == EXCERPT_CHARS {
            out.push('…');
            break;
        }
        match ch {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\u{200b}'..='\u{200f}'
            | '\u{202a}'..='\u{202e}'
            | '\u{2066}'..='\u{2069}'
            | '\u{feff}' => out.push_str(&ch.escape_unicode().to_string()),
            c if c.is_control() => out.push_str(&c.escape_default().to_string()),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// A parameter's values, checked against its declared type when parsed.
#[derive(Clone, Debug)]
pub enum Value {
    Nums(Vec<f64>),
    Strs(Vec<String>),
    Bools(Vec<bool>),
}

#[derive(Debug)]
pub struct Param {
    pub ty: String,
    pub name: String,
    pub value: Value,
    pub line: usize,
    used: Cell<bool>,
}

/// A directive's parameter list; each lookup marks the parameter used, and what was never
/// looked up is reported by [`Params::unused`].
#[derive(Debug, Default)]
pub struct Params {
    pub list: Vec<Param>,
}
impl Param {
    /// A parameter of type `ty` (pbrt-v4's type names: `float`, `rgb`, `string`, …) and
    /// `name`, not used yet.
    pub fn new(ty: &str, name: &str, value: Value, line: usize) -> Param {
        Param {
            ty: ty.into(),
            name: name.into(),
            value,
            line,
            used: Cell::new(false),
        }
    }
}

impl Params {
    /// The parameter `name` if its type is one of `types` (marked used either way).
    pub fn get(&self, name: &str, types: &[&str]) -> Option<&Param> {
        let p = self.list.iter().rev().find(|p| p.name == name)?;
        if !types.contains(&p.ty.as_str()) {
            return None;
        }
        p.used.set(true);
        Some(p)
    }

    pub fn nums(&self, name: &str, types: &[&str]) -> Option<&[f64]> {
        match &self.get(name, types)?.value {
            Value::Nums(v) => Some(v),
            _ => None,
        }
    }

    /// The first value of a `float` parameter.
    pub fn float(&self, name: &str) -> Option<f64> {
        self.nums(name, &["float"])?.first().copied()
    }

    pub fn float_or(&self, name: &str, default: f64) -> f64 {
        self.float(name).unwrap_or(default)
    }

    pub fn int(&self, name: &str) -> Option<f64> {
        self.nums(name, &["integer"])?.first().copied()
    }

    pub fn string(&self, name: &str) -> Option<&str> {
        match &self.get(name, &["string", "texture"])?.value {
            Value::Strs(v) => v.first().map(String::as_str),
            _ => None,
        }
    }

    pub fn bool_or(&self, name: &str, default: bool) -> bool {
        match self.get(name, &["bool"]).map(|p| &p.value) {
            Some(Value::Bools(v)) => v.first().copied().unwrap_or(default),
            _ => default,
        }
    }

    /// A 3-vector parameter (`point3`, `vector3`, `normal`, …).
    pub fn vec3(&self, name: &str) -> Option<glam::DVec3> {
        let v = self.nums(
            name,
            &["point3", "point", "vector3", "vector", "normal3", "normal"],
        )?;
        (v.len() == 3).then(|| glam::DVec3::new(v[0], v[1], v[2]))
    }

    /// Bytes the parameters' numbers take.
    pub fn bytes(&self) -> u64 {
        self.list
            .iter()
            .map(|p| match &p.value {
                Value::Nums(v) => 8 * v.len() as u64,
                Value::Strs(v) => v.iter().map(|s| 24 + s.len() as u64).sum(),
                Value::Bools(v) => v.len() as u64,
            })
            .sum()
    }

    /// Mark a parameter as consumed without reading it (accepted and deliberately unused).
    pub fn ignore(&self, name: &str) {
        for p in self.list.iter().filter(|p| p.name == name) {
            p.used.set(true);
        }
    }

    /// Parameters never looked up, as `(line, "type name")`.
    pub fn unused(&self) -> impl Iterator<Item = (usize, String)> + '_ {
        self.list
            .iter()
            .filter(|p| !p.used.get())
            .map(|p| (p.line, format!("{} {}", p.ty, p.name)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn excerpts_are_short_and_escaped() {
        assert_eq!(excerpt("a\u{1b}[31m\"b"), "\"a\\u{1b}[31m\\\"b\"");
        let long = excerpt(&"x".repeat(1000));
        assert_eq!(long.chars().count(), EXCERPT_CHARS + 3);
    }
}
