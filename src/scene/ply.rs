//! PLY triangle meshes (Turk's polygon file format, as pbrt-v4's `plymesh` shape reads
//! it): `ascii`, `binary_little_endian` and `binary_big_endian` bodies; vertex `x y z`,
//! optional `nx ny nz` and texture coordinates (`u v`, `s t`, `texture_u texture_v` or
//! `texture_s texture_t`); faces as a `vertex_indices` (or `vertex_index`) list, polygons
//! of more than three vertices split into a fan (a quad into two triangles). Other
//! elements and properties are read and skipped.
//!
//! The reader never trusts a count: an element's declared size must fit in the bytes that
//! remain before anything is allocated for it, so a short file declaring billions of
//! vertices is an error, not an allocation.

use crate::scene::import::params::excerpt;
use crate::util::error::{line_of, Error, Result};
use glam::{Vec2, Vec3};
use std::path::Path;

/// One PLY file's triangles, in the file's own coordinates.
#[derive(Clone, Debug, Default)]
pub struct PlyMesh {
    pub positions: Vec<Vec3>,
    /// Per-vertex normals when the file has `nx ny nz`.
    pub normals: Option<Vec<Vec3>>,
    /// Per-vertex texture coordinates when the file has them.
    pub uvs: Option<Vec<Vec2>>,
    pub triangles: Vec<[u32; 3]>,
}

impl PlyMesh {
    /// Bytes its arrays take.
    pub fn bytes(&self) -> u64 {
        let n = self.positions.len() as u64;
        12 * n
            + self.normals.as_ref().map_or(0, |v| 12 * v.len() as u64)
            + self.uvs.as_ref().map_or(0, |v| 8 * v.len() as u64)
            + 12 * self.triangles.len() as u64
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
enum Ty {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Ty {
    fn parse(s: &str) -> Option<Ty> {
        Some(match s {
            "char" | "int8" => Ty::I8,
            "uchar" | "uint8" => Ty::U8,
            "short" | "int16" => Ty::I16,
            "ushort" | "uint16" => Ty::U16,
            "int" | "int32" => Ty::I32,
            "uint" | "uint32" => Ty::U32,
            "float" | "float32" => Ty::F32,
            "double" | "float64" => Ty::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Ty::I8 | Ty::U8 => 1,
            Ty::I16 | Ty::U16 => 2,
            Ty::I32 | Ty::U32 | Ty::F32 => 4,
            Ty::F64 => 8,
        }
    }
}

#[derive(Debug)]
enum Prop {
    Scalar(Ty, String),
    List(Ty, Ty, String),
}

#[derive(Debug)]
struct Element {
    name: String,
    count: usize,
    props: Vec<Prop>,
}

#[derive(Clone, Copy, PartialEq)]
enum Format {
    Ascii,
    Little,
    Big,
}

/// The body's values, read one at a time as `f64` (exact for every PLY integer type).
struct Body<'a> {
    path: &'a Path,
    bytes: &'a [u8],
    pos: usize,
    format: Format,
    /// Lines of the header before the body (for the body's line numbers).
    header_lines: usize,
}

impl Body<'_> {
    fn error(&self, msg: impl Into<String>) -> Error {
        let line = (self.format == Format::Ascii).then(|| {
            let text = String::from_utf8_lossy(&self.bytes[..self.pos.min(self.bytes.len())]);
            self.header_lines + line_of(&text, text.len())
        });
        Error::input(self.path, line, msg.into())
    }

    fn remaining(&self) -> usize {
        self.bytes.len().saturating_sub(self.pos)
    }

    fn value(&mut self, ty: Ty) -> Result<f64> {
        match self.format {
            Format::Ascii => {
                let b = self.bytes;
                while self.pos < b.len() && b[self.pos].is_ascii_whitespace() {
                    self.pos += 1;
                }
                let start = self.pos;
                while self.pos < b.len() && !b[self.pos].is_ascii_whitespace() {
                    self.pos += 1;
                }
                if start == self.pos {
                    return Err(self.error("file ends before the data its header declares"));
                }
                let word = std::str::from_utf8(&b[start..self.pos]).unwrap_or("?");
                let v: f64 = word
                    .parse()
                    .map_err(|_| self.error(format!("{} is not a number", excerpt(word))))?;
                Ok(v)
            }
            Format::Little | Format::Big => {
                let n = ty.size();
                let Some(raw) = self.bytes.get(self.pos..self.pos + n) else {
                    return Err(self.error("file ends before the data its header declares"));
                };
                self.pos += n;
                let mut a = [0u8; 8];
                a[..n].copy_from_slice(raw);
                if self.format == Format::Big {
                    a[..n].reverse();
                }
                Ok(match ty {
                    Ty::I8 => f64::from(a[0] as i8),
                    Ty::U8 => f64::from(a[0]),
                    Ty::I16 => f64::from(i16::from_le_bytes([a[0], a[1]])),
                    Ty::U16 => f64::from(u16::from_le_bytes([a[0], a[1]])),
                    Ty::I32 => f64::from(i32::from_le_bytes([a[0], a[1], a[2], a[3]])),
                    Ty::U32 => f64::from(u32::from_le_bytes([a[0], a[1], a[2], a[3]])),
                    Ty::F32 => f64::from(f32::from_le_bytes([a[0], a[1], a[2], a[3]])),
                    Ty::F64 => f64::from_le_bytes(a),
                })
            }
        }
    }

    /// A list's length: a non-negative integer no larger than the bytes left.
    fn length(&mut self, ty: Ty) -> Result<usize> {
        let n = self.value(ty)?;
        if !(n >= 0.0 && n.fract() == 0.0 && n <= self.remaining() as f64) {
            return Err(self.error(format!("list length {n} is invalid or beyond the file")));
        }
        Ok(n as usize)
    }
}

/// Reads the PLY file at `path`.
pub fn read(path: &Path) -> Result<PlyMesh> {
    let bytes = crate::util::input::read(path)?;
    parse(path, &bytes)
}

/// [`read`] for the scene statement at `at` (file and line) that loads the mesh: an error
/// names that statement, then the PLY file and what is wrong in it.
pub fn read_for(path: &Path, at: &(std::path::PathBuf, usize)) -> Result<PlyMesh> {
    read(path).map_err(|e| Error::input(&at.0, Some(at.1), format!("mesh: {e}")))
}

/// Parses PLY `bytes`; errors name `path` (and the header line, or the body line of an
/// ASCII file).
pub fn parse(path: &Path, bytes: &[u8]) -> Result<PlyMesh> {
    let (format, elements, body) = header(path, bytes)?;
    let mut b = Body {
        path,
        bytes: &bytes[body..],
        pos: 0,
        format,
        header_lines: bytes[..body].iter().filter(|&&c| c == b'\n').count(),
    };
    let mut mesh = PlyMesh::default();
    let mut vertex_count = None;
    for el in &elements {
        // The least each instance takes: one byte per ASCII value (and its separator),
        // the scalar sizes (and list counts) of a binary body.
        let least: usize = el
            .props
            .iter()
            .map(|p| match (format, p) {
                (Format::Ascii, _) => 2,
                (_, Prop::Scalar(t, _)) | (_, Prop::List(t, _, _)) => t.size(),
            })
            .sum::<usize>()
            .max(1);
        if el.count.saturating_mul(least) > b.remaining() + 1 {
            return Err(b.error(format!(
                "header declares {} {} elements, more than the {} bytes left can hold",
                el.count,
                el.name,
                b.remaining()
            )));
        }
        match el.name.as_str() {
            "vertex" => {
                read_vertices(&mut b, el, &mut mesh)?;
                vertex_count = Some(el.count);
            }
            "face" => {
                let Some(nv) = vertex_count else {
                    return Err(b.error("face element before the vertex element"));
                };
                read_faces(&mut b, el, nv, &mut mesh)?;
            }
            _ => {
                for _ in 0..el.count {
                    for p in &el.props {
                        skip(&mut b, p)?;
                    }
                }
            }
        }
    }
    if vertex_count.is_none() {
        return Err(Error::input(path, None, "PLY file has no vertex element"));
    }
    Ok(mesh)
}

fn skip(b: &mut Body<'_>, p: &Prop) -> Result<()> {
    match p {
        Prop::Scalar(t, _) => {
            b.value(*t)?;
        }
        Prop::List(ct, it, _) => {
            let n = b.length(*ct)?;
            for _ in 0..n {
                b.value(*it)?;
            }
        }
    }
    Ok(())
}

fn read_vertices(b: &mut Body<'_>, el: &Element, mesh: &mut PlyMesh) -> Result<()> {
    let find = |names: &[&str]| {
        el.props
            .iter()
            .position(|p| matches!(p, Prop::Scalar(_, n) if names.contains(&n.as_str())))
    };
    let (Some(x), Some(y), Some(z)) = (find(&["x"]), find(&["y"]), find(&["z"])) else {
        return Err(b.error("vertex element lacks x, y or z"));
    };
    let normal = match (find(&["nx"]), find(&["ny"]), find(&["nz"])) {
        (Some(a), Some(b), Some(c)) => Some([a, b, c]),
        _ => None,
    };
    let uv = match (
        find(&["u", "s", "texture_u", "texture_s"]),
        find(&["v", "t", "texture_v", "texture_t"]),
    ) {
        (Some(a), Some(b)) => Some([a, b]),
        _ => None,
    };
    mesh.positions = Vec::with_capacity(el.count);
    let mut normals = normal.map(|_| Vec::with_capacity(el.count));
    let mut uvs = uv.map(|_| Vec::with_capacity(el.count));
    let mut vals = vec![0.0f64; el.props.len()];
    for _ in 0..el.count {
        for (k, p) in el.props.iter().enumerate() {
            match p {
                Prop::Scalar(t, _) => vals[k] = b.value(*t)?,
                list => skip(b, list)?,
            }
        }
        let v = |i: usize| vals[i] as f32;
        let p = Vec3::new(v(x), v(y), v(z));
        if !p.is_finite() {
            return Err(b.error(format!(
                "vertex {} position is not finite",
                mesh.positions.len()
            )));
        }
        mesh.positions.push(p);
        if let (Some(ns), Some([a, bb, c])) = (normals.as_mut(), normal) {
            ns.push(Vec3::new(v(a), v(bb), v(c)));
        }
        if let (Some(ts), Some([a, bb])) = (uvs.as_mut(), uv) {
            ts.push(Vec2::new(v(a), v(bb)));
        }
    }
    mesh.normals = normals;
    mesh.uvs = uvs;
    Ok(())
}

fn read_faces(b: &mut Body<'_>, el: &Element, nv: usize, mesh: &mut PlyMesh) -> Result<()> {
    let Some(list) = el.props.iter().position(
        |p| matches!(p, Prop::List(_, _, n) if n == "vertex_indices" || n == "vertex_index"),
    ) else {
        return Err(b.error("face element has no vertex_indices list"));
    };
    mesh.triangles.reserve(el.count);
    let mut poly = Vec::new();
    for f in 0..el.count {
        for (k, p) in el.props.iter().enumerate() {
            let Prop::List(ct, it, _) = p else {
                skip(b, p)?;
                continue;
            };
            if k != list {
                skip(b, p)?;
                continue;
            }
            let n = b.length(*ct)?;
            poly.clear();
            for _ in 0..n {
                let i = b.value(*it)?;
                if !(i >= 0.0 && i.fract() == 0.0 && (i as usize) < nv) {
                    return Err(b.error(format!(
                        "face {f} refers to vertex {i}, but there are {nv} vertices"
                    )));
                }
                poly.push(i as u32);
            }
            if n < 3 {
                return Err(b.error(format!("face {f} has {n} vertices (at least 3 needed)")));
            }
            for j in 1..n - 1 {
                mesh.triangles.push([poly[0], poly[j], poly[j + 1]]);
            }
        }
    }
    Ok(())
}

/// Parses the header: the body's format, its elements, and the byte offset where it starts.
fn header(path: &Path, bytes: &[u8]) -> Result<(Format, Vec<Element>, usize)> {
    let err = |line: usize, msg: String| Error::input(path, Some(line), msg);
    let mut pos = 0;
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    let mut line_no = 0;
    loop {
        line_no += 1;
        let Some(len) = bytes[pos..].iter().position(|&c| c == b'\n') else {
            return Err(err(line_no, "header has no end_header line".into()));
        };
        let raw = &bytes[pos..pos + len];
        pos += len + 1;
        let line = std::str::from_utf8(raw)
            .map_err(|_| err(line_no, "header line is not text".into()))?
            .trim();
        let words: Vec<&str> = line.split_whitespace().collect();
        match words.as_slice() {
            [] => {}
            ["ply"] if line_no == 1 => {}
            _ if line_no == 1 => return Err(err(1, "not a PLY file (no `ply` line)".into())),
            ["comment", ..] | ["obj_info", ..] => {}
            ["format", f, _] => {
                format = Some(match *f {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::Little,
                    "binary_big_endian" => Format::Big,
                    other => {
                        return Err(err(
                            line_no,
                            format!("unknown PLY format {}", excerpt(other)),
                        ))
                    }
                })
            }
            ["element", name, count] => {
                let count: usize = count.parse().map_err(|_| {
                    err(
                        line_no,
                        format!("element count {} is not a count", excerpt(count)),
                    )
                })?;
                elements.push(Element {
                    name: name.to_string(),
                    count,
                    props: Vec::new(),
                });
            }
            ["property", "list", ct, it, name] => {
                let (Some(ct), Some(it)) = (Ty::parse(ct), Ty::parse(it)) else {
                    return Err(err(
                        line_no,
                        format!("unknown list types in {}", excerpt(line)),
                    ));
                };
                if matches!(ct, Ty::F32 | Ty::F64) {
                    return Err(err(
                        line_no,
                        "a list length must have an integer type".into(),
                    ));
                }
                let Some(el) = elements.last_mut() else {
                    return Err(err(line_no, "property before any element".into()));
                };
                el.props.push(Prop::List(ct, it, name.to_string()));
            }
            ["property", ty, name] => {
                let Some(t) = Ty::parse(ty) else {
                    return Err(err(
                        line_no,
                        format!("unknown property type {}", excerpt(ty)),
                    ));
                };
                let Some(el) = elements.last_mut() else {
                    return Err(err(line_no, "property before any element".into()));
                };
                el.props.push(Prop::Scalar(t, name.to_string()));
            }
            ["end_header"] => {
                let Some(f) = format else {
                    return Err(err(line_no, "header has no format line".into()));
                };
                return Ok((f, elements, pos));
            }
            _ => {
                return Err(err(
                    line_no,
                    format!("unexpected header line {}", excerpt(line)),
                ))
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_ok(bytes: &[u8]) -> PlyMesh {
        parse(Path::new("t.ply"), bytes).expect("valid PLY")
    }

    #[test]
    fn ascii_quad_splits_into_two_triangles() {
        let text = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\n\
                    property float z\nproperty float u\nproperty float v\nelement face 1\n\
                    property list uchar int vertex_indices\nend_header\n\
                    0 0 0 0 0\n1 0 0 1 0\n1 1 0 1 1\n0 1 0 0 1\n4 0 1 2 3\n";
        let m = parse_ok(text.as_bytes());
        assert_eq!(m.positions.len(), 4);
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3]]);
        assert_eq!(m.uvs.as_ref().map(|u| u[2]), Some(Vec2::new(1.0, 1.0)));
        assert!(m.normals.is_none());
    }

    fn binary(big: bool) -> Vec<u8> {
        let fmt = if big { "big" } else { "little" };
        let mut b = format!(
            "ply\nformat binary_{fmt}_endian 1.0\ncomment test\nelement vertex 3\n\
             property float x\nproperty float y\nproperty float z\nproperty double nx\n\
             property double ny\nproperty double nz\nelement face 1\n\
             property list uchar uint vertex_indices\nend_header\n"
        )
        .into_bytes();
        for p in [[0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]] {
            for c in p {
                b.extend(if big {
                    c.to_be_bytes()
                } else {
                    c.to_le_bytes()
                });
            }
            for c in [0f64, 0.0, 1.0] {
                b.extend(if big {
                    c.to_be_bytes()
                } else {
                    c.to_le_bytes()
                });
            }
        }
        b.push(3);
        for i in [0u32, 1, 2] {
            b.extend(if big {
                i.to_be_bytes()
            } else {
                i.to_le_bytes()
            });
        }
        b
    }

    #[test]
    fn binary_little_and_big_endian_agree() {
        for big in [false, true] {
            let m = parse_ok(&binary(big));
            assert_eq!(m.positions[2], Vec3::new(0.0, 2.0, 0.0));
            assert_eq!(m.normals.as_ref().map(|n| n[1]), Some(Vec3::Z));
            assert_eq!(m.triangles, vec![[0, 1, 2]]);
        }
    }

    #[test]
    fn hostile_inputs_are_errors_naming_the_file() {
        let good = binary(false);
        for cut in [10, good.len() / 2, good.len() - 1] {
            let e = parse(Path::new("cut.ply"), &good[..cut]).unwrap_err();
            assert!(e.to_string().contains("cut.ply"), "{e}");
        }
        let huge = "ply\nformat binary_little_endian 1.0\nelement vertex 4000000000\n\
                    property float x\nproperty float y\nproperty float z\nend_header\n";
        let e = parse(Path::new("huge.ply"), huge.as_bytes()).unwrap_err();
        assert!(e.to_string().contains("4000000000"), "{e}");
        let bad_index = "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n\
                         property float y\nproperty float z\nelement face 1\n\
                         property list uchar int vertex_indices\nend_header\n0 0 0\n3 0 0 7\n";
        let e = parse(Path::new("i.ply"), bad_index.as_bytes()).unwrap_err();
        assert!(e.to_string().contains("i.ply:11"), "{e}");
    }
}
