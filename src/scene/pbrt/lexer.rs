//! Tokens and parameter lists of the pbrt-v4 scene format ("File Format" documentation:
//! statements are a directive name followed by arguments; `#` starts a comment; a
//! parameter is a quoted `"type name"` followed by one value or a bracketed list).
//!
//! The [`Cursor`] reads tokens from the file's text as they are asked for, so tokenizing
//! holds nothing but the text; a bracketed list is counted before its values are read, so
//! that what they will take is checked against memory before it is allocated (a 48 MB
//! mesh is 48 MB of text and about as much again of numbers, not nine times the file).

use crate::scene::import::params::{excerpt, Param, Params, Value};
use crate::util::error::{Error, Result};
use std::path::PathBuf;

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

/// What one token is, by byte range of the text (no allocation).
#[derive(Clone, Copy, PartialEq)]
enum Raw {
    Word(usize, usize),
    Str(usize, usize),
    Open,
    Close,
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

/// Bytes a list of `count` values that are not all numbers takes once read (a token, then
/// a `String`, per value and twice the bytes of its strings), for the memory check before
/// it is read.
fn list_bytes(count: u64, string_bytes: u64) -> u64 {
    let per = std::mem::size_of::<Tok>() + std::mem::size_of::<String>();
    count
        .saturating_mul(per as u64)
        .saturating_add(string_bytes.saturating_mul(2))
}

/// A cursor over one file's text, tokenizing as it goes.
pub struct Cursor {
    pub path: PathBuf,
    text: String,
    /// Byte offset of the next unread character, and its line.
    pos: usize,
    at_line: usize,
    /// The next token and its line, once peeked.
    next: Option<(Tok, usize)>,
    /// The line of the token read last.
    last: usize,
}

impl Cursor {
    /// A cursor at the start of `text` (the contents of `path`); a UTF-8 byte-order mark
    /// there is skipped, as editors on Windows write one.
    pub fn new(path: PathBuf, text: String) -> Cursor {
        let pos = if text.starts_with('\u{feff}') { 3 } else { 0 };
        Cursor {
            path,
            text,
            pos,
            at_line: 1,
            next: None,
            last: 1,
        }
    }

    /// Bytes of text this cursor holds.
    pub fn text_len(&self) -> usize {
        self.text.len()
    }

    /// The raw token at `pos` (at line `line`): the token, the offset after it and its
    /// line; `None` at the end of the text.
    fn raw(&self, mut pos: usize, mut line: usize) -> Result<Option<(Raw, usize, usize)>> {
        let b = self.text.as_bytes();
        loop {
            let Some(&c) = b.get(pos) else {
                return Ok(None);
            };
            match c {
                b'\n' => {
                    line += 1;
                    pos += 1;
                }
                _ if c.is_ascii_whitespace() => pos += 1,
                b'#' => {
                    while pos < b.len() && b[pos] != b'\n' {
                        pos += 1;
                    }
                }
                b'[' => return Ok(Some((Raw::Open, pos + 1, line))),
                b']' => return Ok(Some((Raw::Close, pos + 1, line))),
                b'"' => {
                    let start = pos + 1;
                    let end = b[start..]
                        .iter()
                        .position(|&c| c == b'"' || c == b'\n')
                        .map(|k| start + k);
                    let Some(end) = end.filter(|&e| b[e] == b'"') else {
                        return Err(Error::input(&self.path, Some(line), "unterminated string"));
                    };
                    if end - start > MAX_WORD {
                        return Err(Error::input(&self.path, Some(line), "string too long"));
                    }
                    return Ok(Some((Raw::Str(start, end), end + 1, line)));
                }
                _ => {
                    let start = pos;
                    while pos < b.len()
                        && !b[pos].is_ascii_whitespace()
                        && !b"[]\"#".contains(&b[pos])
                    {
                        pos += 1;
                    }
                    if pos - start > MAX_WORD {
                        return Err(Error::input(&self.path, Some(line), "word too long"));
                    }
                    return Ok(Some((Raw::Word(start, pos), pos, line)));
                }
            }
        }
    }

    /// The token of a raw word or string.
    fn token(&self, raw: Raw, line: usize) -> Result<Tok> {
        Ok(match raw {
            Raw::Open => Tok::Open,
            Raw::Close => Tok::Close,
            Raw::Str(a, b) => Tok::Str(self.text[a..b].to_string()),
            Raw::Word(a, b) => {
                let word = &self.text[a..b];
                match number(word) {
                    Some(Ok(v)) => Tok::Num(v),
                    Some(Err(())) => {
                        return Err(Error::input(
                            &self.path,
                            Some(line),
                            format!("{} is not a number", excerpt(word)),
                        ))
                    }
                    None => Tok::Word(word.to_string()),
                }
            }
        })
    }

    fn fill(&mut self) -> Result<()> {
        if self.next.is_none() {
            if let Some((raw, pos, line)) = self.raw(self.pos, self.at_line)? {
                let tok = self.token(raw, line)?;
                self.pos = pos;
                self.at_line = line;
                self.next = Some((tok, line));
            }
        }
        Ok(())
    }

    pub fn peek(&mut self) -> Result<Option<&Tok>> {
        self.fill()?;
        Ok(self.next.as_ref().map(|t| &t.0))
    }

    /// The line of the token read last (of the first before any is read).
    pub fn line(&self) -> usize {
        self.last
    }

    /// The line of the next token (or of the last, at the end).
    pub fn peek_line(&mut self) -> Result<usize> {
        self.fill()?;
        Ok(self.next.as_ref().map_or(self.last, |t| t.1))
    }

    pub fn bump(&mut self) -> Result<Option<Tok>> {
        self.fill()?;
        Ok(self.next.take().map(|(t, line)| {
            self.last = line;
            t
        }))
    }

    pub fn error(&self, msg: impl Into<String>) -> Error {
        Error::input(&self.path, Some(self.line()), msg.into())
    }

    pub fn string(&mut self, what: &str) -> Result<String> {
        match self.bump()? {
            Some(Tok::Str(s)) => Ok(s),
            _ => Err(self.error(format!("expected {what} (a quoted string)"))),
        }
    }

    /// `n` numbers, optionally inside brackets.
    pub fn numbers(&mut self, n: usize, what: &str) -> Result<Vec<f64>> {
        let bracket = self.peek()? == Some(&Tok::Open);
        if bracket {
            self.bump()?;
        }
        let mut v = Vec::with_capacity(n);
        for _ in 0..n {
            match self.bump()? {
                Some(Tok::Num(x)) => v.push(x),
                _ => return Err(self.error(format!("{what} needs {n} numbers"))),
            }
        }
        if bracket && self.bump()? != Some(Tok::Close) {
            return Err(self.error(format!("{what}: expected ']' after {n} numbers")));
        }
        Ok(v)
    }

    /// Counts the values of the list whose `[` was read last, up to its `]`, without
    /// reading them: `(values, bytes of strings)`.
    fn count_list(&self, what: &str) -> Result<(u64, u64)> {
        let (mut pos, mut line) = (self.pos, self.at_line);
        let (mut count, mut bytes) = (0u64, 0u64);
        loop {
            match self.raw(pos, line)? {
                Some((Raw::Close, _, _)) => return Ok((count, bytes)),
                Some((r @ (Raw::Word(..) | Raw::Str(..)), p, l)) => {
                    if let Raw::Str(a, b) = r {
                        bytes += (b - a) as u64;
                    }
                    count += 1;
                    (pos, line) = (p, l);
                }
                _ => {
                    return Err(Error::input(
                        &self.path,
                        Some(line),
                        format!("parameter {what}: missing ']'"),
                    ))
                }
            }
        }
    }

    /// The parameter list that follows a directive's fixed arguments. Before a bracketed
    /// list's values are read, `reserve(what, bytes)` is asked whether the `bytes` they
    /// and the lists before them in this parameter list will take fit in memory.
    pub fn params(&mut self, reserve: &mut dyn FnMut(&str, u64) -> Result<()>) -> Result<Params> {
        let mut list = Vec::new();
        let mut before = 0u64;
        while let Some(Tok::Str(_)) = self.peek()? {
            let line = self.peek_line()?;
            let Some(Tok::Str(decl)) = self.bump()? else {
                break;
            };
            let mut words = decl.split_whitespace();
            let (Some(ty), Some(name), None) = (words.next(), words.next(), words.next()) else {
                return Err(self.error(format!(
                    "expected a parameter \"type name\", got {}",
                    excerpt(&decl)
                )));
            };
            let (ty, name) = (ty.to_string(), name.to_string());
            let quoted = excerpt(&format!("{ty} {name}"));
            // pbrt-v4 refuses a parameter list that names a parameter twice.
            if let Some(first) = list.iter().find(|p: &&Param| p.name == name) {
                return Err(Error::input(
                    &self.path,
                    Some(line),
                    format!(
                        "parameter {quoted} given twice (first on line {})",
                        first.line
                    ),
                ));
            }
            let numeric = NUMERIC.contains(&ty.as_str());
            let path = self.path.clone();
            let bad = || {
                Error::input(
                    &path,
                    Some(line),
                    format!("parameter {quoted}: values of the wrong kind"),
                )
            };
            let mut vals = Vec::new();
            let mut nums = Vec::new();
            if self.peek()? == Some(&Tok::Open) {
                self.bump()?;
                let (count, bytes) = self.count_list(&quoted)?;
                let need = if numeric {
                    count.saturating_mul(8)
                } else {
                    list_bytes(count, bytes)
                };
                before = before.saturating_add(need);
                reserve(&format!("parameter values up to {quoted}"), before)?;
                if numeric {
                    nums.reserve_exact(count as usize);
                } else {
                    vals.reserve_exact(count as usize);
                }
                loop {
                    match self.bump()? {
                        Some(Tok::Close) => break,
                        Some(Tok::Num(x)) if numeric => nums.push(x),
                        Some(_) if numeric => return Err(bad()),
                        Some(t @ (Tok::Num(_) | Tok::Str(_) | Tok::Word(_))) => vals.push(t),
                        _ => return Err(self.error(format!("parameter {quoted}: missing ']'"))),
                    }
                }
            } else {
                match self.bump()? {
                    Some(Tok::Num(x)) if numeric => nums.push(x),
                    Some(_) if numeric => return Err(bad()),
                    Some(t @ (Tok::Num(_) | Tok::Str(_) | Tok::Word(_))) => vals.push(t),
                    _ => return Err(self.error(format!("parameter {quoted} has no value"))),
                }
            }
            let strs = |vals: &[Tok]| -> Option<Vec<String>> {
                vals.iter()
                    .map(|t| match t {
                        Tok::Str(s) => Some(s.clone()),
                        _ => None,
                    })
                    .collect()
            };
            let value = if numeric {
                Value::Nums(nums)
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
                let n: Option<Vec<f64>> = vals
                    .iter()
                    .map(|t| match t {
                        Tok::Num(x) => Some(*x),
                        _ => None,
                    })
                    .collect();
                match n {
                    Some(n) => Value::Nums(n),
                    None => Value::Strs(strs(&vals).ok_or_else(bad)?),
                }
            } else {
                Value::Strs(strs(&vals).ok_or_else(bad)?)
            };
            list.push(Param::new(&ty, &name, value, line));
        }
        Ok(Params { list })
    }
}

/// A word that starts like a number (a digit, a sign or a point) is one or is an error
/// (`Some(Err)`); any other word is not a number (`None`).
fn number(word: &str) -> Option<std::result::Result<f64, ()>> {
    let first = *word.as_bytes().first()?;
    if first.is_ascii_digit() || matches!(first, b'-' | b'+' | b'.') {
        Some(word.parse().map_err(|_| ()))
    } else {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn free(_: &str, _: u64) -> Result<()> {
        Ok(())
    }

    #[test]
    fn tokens_parameters_and_lines() {
        let text =
            "# c\nShape \"sphere\" \"float radius\" 2\n  \"bool x\" [ true ] \"rgb L\" [1 2 3]\n";
        let mut c = Cursor::new("a.pbrt".into(), text.into());
        assert_eq!(c.peek_line().expect("line"), 2);
        assert_eq!(c.bump().expect("tok"), Some(Tok::Word("Shape".into())));
        assert_eq!(c.line(), 2);
        assert_eq!(c.string("type").expect("type"), "sphere");
        let p = c.params(&mut free).expect("params");
        assert_eq!(p.float("radius"), Some(2.0));
        assert!(p.bool_or("x", false));
        assert_eq!(p.list[2].line, 3);
        let unused: Vec<_> = p.unused().collect();
        assert_eq!(unused, vec![(3, "rgb L".to_string())]);
    }

    #[test]
    fn malformed_text_is_an_error_with_its_line() {
        for (text, line) in [("\n\"abc", 2), ("Shape \"x\" \"float r\" [ 1", 1)] {
            let mut c = Cursor::new("b.pbrt".into(), text.into());
            let r = c
                .bump()
                .and_then(|_| c.bump())
                .and_then(|_| c.params(&mut free).map(|_| ()));
            let e = r.expect_err("malformed");
            assert!(e.to_string().contains(&format!("b.pbrt:{line}")), "{e}");
        }
    }

    #[test]
    fn a_byte_order_mark_is_skipped() {
        let mut c = Cursor::new("c.pbrt".into(), "\u{feff}WorldBegin\n".into());
        assert_eq!(c.bump().expect("tok"), Some(Tok::Word("WorldBegin".into())));
    }

    #[test]
    fn lists_are_sized_before_they_are_read() {
        let mut c = Cursor::new(
            "d.pbrt".into(),
            "\"float v\" [ 1 2 3 ] \"string s\" [ \"ab\" ]".into(),
        );
        let mut asked = Vec::new();
        c.params(&mut |what, bytes| {
            asked.push((what.to_string(), bytes));
            Ok(())
        })
        .expect("params");
        assert_eq!(
            asked[0],
            ("parameter values up to \"float v\"".to_string(), 24)
        );
        assert_eq!(asked[1].0, "parameter values up to \"string s\"");
        assert!(asked[1].1 >= 24 + 2);
    }
}
