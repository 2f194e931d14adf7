//! Tokens and parameter lists of the pbrt-v4 scene format ("File Format" documentation:
//! statements are a directive name followed by arguments; `#` starts a comment; a
//! parameter is a quoted `"type name"` followed by one value or a bracketed list).

use crate::error::{Error, Result};
use std::cell::Cell;
use std::path::{Path, PathBuf};

#[derive(Clone, Debug, PartialEq)]
pub enum Tok {
    /// A bare word: a directive name, or `true`/`false`.
    Word(String),
    Str(String),
    Num(f64),
    Open,
    Close,
}

/// Longest accepted quoted string or bare word, bytes.
const MAX_WORD: usize = 1 << 16;

/// Splits `text` (the contents of `path`) into tokens with their 1-based lines.
pub fn tokenize(path: &Path, text: &str) -> Result<Vec<(Tok, usize)>> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let (mut i, mut line) = (0, 1);
    while i < b.len() {
        let c = b[i];
        match c {
            b'\n' => {
                line += 1;
                i += 1;
            }
            _ if c.is_ascii_whitespace() => i += 1,
            b'#' => {
                while i < b.len() && b[i] != b'\n' {
                    i += 1;
                }
            }
            b'[' => {
                out.push((Tok::Open, line));
                i += 1;
            }
            b']' => {
                out.push((Tok::Close, line));
                i += 1;
            }
            b'"' => {
                let start = i + 1;
                let mut j = start;
                while j < b.len() && b[j] != b'"' && b[j] != b'\n' {
                    j += 1;
                }
                if j >= b.len() || b[j] != b'"' {
                    return Err(Error::input(path, Some(line), "unterminated string"));
                }
                if j - start > MAX_WORD {
                    return Err(Error::input(path, Some(line), "string too long"));
                }
                out.push((Tok::Str(text[start..j].to_string()), line));
                i = j + 1;
            }
            _ => {
                let start = i;
                while i < b.len() && !b[i].is_ascii_whitespace() && !b"[]\"#".contains(&b[i]) {
                    i += 1;
                }
                let word = &text[start..i];
                if word.len() > MAX_WORD {
                    return Err(Error::input(path, Some(line), "word too long"));
                }
                let first = word.as_bytes()[0];
                if first.is_ascii_digit() || matches!(first, b'-' | b'+' | b'.') {
                    let v: f64 = word.parse().map_err(|_| {
                        Error::input(path, Some(line), format!("{word:?} is not a number"))
                    })?;
                    out.push((Tok::Num(v), line));
                } else {
                    out.push((Tok::Word(word.to_string()), line));
                }
            }
        }
    }
    Ok(out)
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
    /// A parameter built by another importer (the Mitsuba one hands its properties to the
    /// pbrt material and light mapping this way).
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

/// Numeric types; every other type holds strings (`string`, `texture`), booleans, or
/// either numbers or a name (`spectrum`).
const NUMERIC: &[&str] = &[
    "integer",
    "float",
    "point2",
    "vector2",
    "point3",
    "vector3",
    "normal3",
    "normal",
    "point",
    "vector",
    "rgb",
    "color",
    "blackbody",
];

/// A cursor over one file's tokens.
pub struct Cursor {
    pub path: PathBuf,
    toks: Vec<(Tok, usize)>,
    pos: usize,
}

impl Cursor {
    pub fn new(path: PathBuf, toks: Vec<(Tok, usize)>) -> Cursor {
        Cursor { path, toks, pos: 0 }
    }

    pub fn peek(&self) -> Option<&Tok> {
        self.toks.get(self.pos).map(|t| &t.0)
    }

    /// The line of the token read last (of the first before any is read).
    pub fn line(&self) -> usize {
        self.toks
            .get(self.pos.saturating_sub(1))
            .or(self.toks.last())
            .map_or(1, |t| t.1)
    }

    /// The line of the next token (or of the last, at the end).
    pub fn peek_line(&self) -> usize {
        self.toks
            .get(self.pos)
            .or(self.toks.last())
            .map_or(1, |t| t.1)
    }

    pub fn bump(&mut self) -> Option<Tok> {
        let t = self.toks.get(self.pos).map(|t| t.0.clone());
        self.pos += usize::from(t.is_some());
        t
    }

    pub fn error(&self, msg: impl Into<String>) -> Error {
        Error::input(&self.path, Some(self.line()), msg.into())
    }

    pub fn string(&mut self, what: &str) -> Result<String> {
        match self.bump() {
            Some(Tok::Str(s)) => Ok(s),
            _ => Err(self.error(format!("expected {what} (a quoted string)"))),
        }
    }

    /// `n` numbers, optionally inside brackets.
    pub fn numbers(&mut self, n: usize, what: &str) -> Result<Vec<f64>> {
        let bracket = self.peek() == Some(&Tok::Open);
        if bracket {
            self.bump();
        }
        let mut v = Vec::with_capacity(n);
        for _ in 0..n {
            match self.bump() {
                Some(Tok::Num(x)) => v.push(x),
                _ => return Err(self.error(format!("{what} needs {n} numbers"))),
            }
        }
        if bracket && self.bump() != Some(Tok::Close) {
            return Err(self.error(format!("{what}: expected ']' after {n} numbers")));
        }
        Ok(v)
    }

    /// The parameter list that follows a directive's fixed arguments.
    pub fn params(&mut self) -> Result<Params> {
        let mut list = Vec::new();
        while let Some(Tok::Str(decl)) = self.peek() {
            let line = self.peek_line();
            let mut words = decl.split_whitespace();
            let (Some(ty), Some(name), None) = (words.next(), words.next(), words.next()) else {
                return Err(self.error(format!("expected a parameter \"type name\", got {decl:?}")));
            };
            let (ty, name) = (ty.to_string(), name.to_string());
            self.bump();
            let mut vals = Vec::new();
            if self.peek() == Some(&Tok::Open) {
                self.bump();
                loop {
                    match self.bump() {
                        Some(Tok::Close) => break,
                        Some(t @ (Tok::Num(_) | Tok::Str(_) | Tok::Word(_))) => vals.push(t),
                        _ => return Err(self.error(format!("parameter {name:?}: missing ']'"))),
                    }
                }
            } else {
                match self.bump() {
                    Some(t @ (Tok::Num(_) | Tok::Str(_) | Tok::Word(_))) => vals.push(t),
                    _ => return Err(self.error(format!("parameter {name:?} has no value"))),
                }
            }
            let bad = || {
                Error::input(
                    &self.path,
                    Some(line),
                    format!("parameter \"{ty} {name}\": values of the wrong kind"),
                )
            };
            let nums = || -> Option<Vec<f64>> {
                vals.iter()
                    .map(|t| match t {
                        Tok::Num(x) => Some(*x),
                        _ => None,
                    })
                    .collect()
            };
            let strs = || -> Option<Vec<String>> {
                vals.iter()
                    .map(|t| match t {
                        Tok::Str(s) => Some(s.clone()),
                        _ => None,
                    })
                    .collect()
            };
            let value = if NUMERIC.contains(&ty.as_str()) {
                Value::Nums(nums().ok_or_else(bad)?)
            } else if ty == "bool" {
                let b: Option<Vec<bool>> = vals
                    .iter()
                    .map(|t| match t {
                        Tok::Word(w) | Tok::Str(w) if w == "true" => Some(true),
                        Tok::Word(w) | Tok::Str(w) if w == "false" => Some(false),
                        _ => None,
                    })
                    .collect();
                Value::Bools(b.ok_or_else(bad)?)
            } else if ty == "spectrum" {
                match nums() {
                    Some(n) => Value::Nums(n),
                    None => Value::Strs(strs().ok_or_else(bad)?),
                }
            } else {
                Value::Strs(strs().ok_or_else(bad)?)
            };
            list.push(Param {
                ty,
                name,
                value,
                line,
                used: Cell::new(false),
            });
        }
        Ok(Params { list })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tokens_parameters_and_lines() {
        let text =
            "# c\nShape \"sphere\" \"float radius\" 2\n  \"bool x\" [ true ] \"rgb L\" [1 2 3]\n";
        let toks = tokenize(Path::new("a.pbrt"), text).expect("tokens");
        let mut c = Cursor::new("a.pbrt".into(), toks);
        assert_eq!(c.peek_line(), 2);
        assert_eq!(c.bump(), Some(Tok::Word("Shape".into())));
        assert_eq!(c.line(), 2);
        assert_eq!(c.string("type").expect("type"), "sphere");
        let p = c.params().expect("params");
        assert_eq!(p.float("radius"), Some(2.0));
        assert!(p.bool_or("x", false));
        assert_eq!(p.list[2].line, 3);
        let unused: Vec<_> = p.unused().collect();
        assert_eq!(unused, vec![(3, "rgb L".to_string())]);
    }

    #[test]
    fn malformed_text_is_an_error_with_its_line() {
        for (text, line) in [("\n\"abc", 2), ("Shape \"x\" \"float r\" [ 1", 1)] {
            let r = tokenize(Path::new("b.pbrt"), text)
                .and_then(|t| Cursor::new("b.pbrt".into(), t).params().map(|_| ()));
            let r = r.and_then(|_| {
                let mut c = Cursor::new("b.pbrt".into(), tokenize(Path::new("b.pbrt"), text)?);
                c.bump();
                c.bump();
                c.params().map(|_| ())
            });
            let e = r.expect_err("malformed");
            assert!(e.to_string().contains(&format!("b.pbrt:{line}")), "{e}");
        }
    }
}
